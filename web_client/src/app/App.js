// The page: wires the API, the three viewports and the page's four parts together —
//   MeshLibrary   (Meshes: stored meshes, uploads, A and B)          src/meshes/
//   NetEditor     (Feature net: picks, chains, feature file, patches) src/features/
//   JobController (Run/Cancel, progress, the job's stream)            src/jobs/
//   MorphPlayer   (the morph view, timeline, tangents, download)      src/morph/
// The parts do not know each other; App hands each the few functions of another it needs and
// connects their events. Exposed as window.polymorph for the end-to-end tests (the getters below
// keep the names those tests read).

import { DracoWorkerDecoder } from '../draco/DracoWorkerDecoder.js';
import { ApiClient } from '../api/ApiClient.js';
import { NetEditor } from '../features/NetEditor.js';
import { JobController } from '../jobs/JobController.js';
import { MeshLibrary } from '../meshes/MeshLibrary.js';
import { MorphPlayer } from '../morph/MorphPlayer.js';
import { GeometryLoader } from '../view/GeometryLoader.js';
import { Viewport } from '../view/Viewport.js';
import { $ } from './dom.js';
import { Messages, errorText } from './Messages.js';
import { namedElements } from './namedElements.js';

export class App {

	constructor( { baseUrl = '', token = null } = {} ) {

		this.api = new ApiClient( baseUrl ).setToken( token );
		this.decoder = new DracoWorkerDecoder().setWorkerLimit( 2 );
		this.geometryLoader = new GeometryLoader().setDracoDecoder( this.decoder );
		this.messages = new Messages( $( 'messages' ) );
		this.viewA = new Viewport( $( 'view-a' ), { name: 'a' } );
		this.viewB = new Viewport( $( 'view-b' ), { name: 'b' } );
		this.viewMorph = new Viewport( $( 'view-morph' ), { name: 'morph', background: 0x181b20 } );
		this.viewA.link( this.viewB ).setLinkEnabled( true );
		this.views = { a: this.viewA, b: this.viewB };
		this.consoleErrors = [];
		const report = {
			info: ( text ) => this.info( text ),
			warn: ( text ) => this.warn( text ),
			error: ( e ) => this.error( e ),
			clear: () => this.messages.clear(),
		};

		this.library = new MeshLibrary( { api: this.api, geometryLoader: this.geometryLoader, views: this.views, report } );
		this.netEditor = new NetEditor( { api: this.api, views: this.views, meshId: ( side ) => this.library.meshId( side ), report } );
		this.player = new MorphPlayer( { view: this.viewMorph, api: this.api, job: () => this.jobs.job, report } );
		this.jobs = new JobController( {
			api: this.api,
			decoder: this.decoder,
			net: this.netEditor,
			player: this.player,
			viewDirection: () => ( this.viewA.surface ? this.viewA.viewDirection().toArray() : null ),
			report,
		} );

		// A new mesh on one side: the previews and decomposition drawn for the old one go. (What
		// else a mesh change does to the net is decided here.)
		this.library.on( 'shown', ( side ) => this.netEditor.meshChanged( side ) );
		this.jobs.on( 'submitting', () => this.netEditor.resetHighlight() );
		this.player.on( 'tangents', ( feature, t ) => this.onTangentsChanged( feature, t ) );

		this.library.bindControls();
		this.netEditor.bindControls();
		this.jobs.bindControls();
		this.player.bindControls();
		this._bindKeys();
		this._lastFrameTime = performance.now();
		requestAnimationFrame( ( t ) => this._loop( t ) );

	}

	/** Shows the stored meshes. (Where a session kept across reloads would be restored.) */
	async start() {

		try {

			await this.library.showStored();

		} catch ( e ) {

			this.error( e );

		}

		return this;

	}

	// ---- what the parts hold, under the names the page has always had ---------------------

	get mesh() {

		return this.library.selected;

	}

	get meshes() {

		return this.library.meshes;

	}

	get net() {

		return this.netEditor.net;

	}

	get session() {

		return this.netEditor.session;

	}

	get decomposition() {

		return this.netEditor.decomposition;

	}

	get highlight() {

		return this.netEditor.highlight;

	}

	get job() {

		return this.jobs.job;

	}

	get stream() {

		return this.jobs.stream;

	}

	get events() {

		return this.jobs.events;

	}

	get trajectoryFramesFrom() {

		return this.jobs.trajectoryFramesFrom;

	}

	get lastTrajectoryUpdateMs() {

		return this.jobs.lastTrajectoryUpdateMs;

	}

	get morph() {

		return this.player.morph;

	}

	get handles() {

		return this.player.handles;

	}

	get playback() {

		return this.player.playback;

	}

	// ---- actions (for the console and the tests) ------------------------------------------

	refreshMeshes() {

		return this.library.refresh();

	}

	upload( side, file ) {

		return this.library.upload( side, file );

	}

	selectMesh( side, id ) {

		return this.library.select( side, id );

	}

	setLinkCameras( on ) {

		this.library.setLinkCameras( on );
		return this;

	}

	setMode( mode ) {

		this.netEditor.setMode( mode );
		return this;

	}

	setTool( tool ) {

		this.netEditor.setTool( tool );
		return this;

	}

	onPick( side, pick ) {

		this.netEditor.pick( side, pick );

	}

	finishChain() {

		this.netEditor.finishChain();

	}

	clearNet() {

		this.netEditor.clear();

	}

	saveFeatures() {

		return this.netEditor.save();

	}

	loadFeatures( text ) {

		this.netEditor.load( text );

	}

	redrawNet() {

		this.netEditor.redraw();

	}

	previewsSettled() {

		return this.netEditor.previewsSettled();

	}

	decompose() {

		return this.netEditor.decompose();

	}

	runJob() {

		return this.jobs.runJob();

	}

	cancelJob() {

		return this.jobs.cancelJob();

	}

	/** A tangent handle was dragged: the feature's trajectory changes and the job recomputes. */
	async onTangentsChanged( feature, t ) {

		try {

			this.netEditor.setTrajectory( feature, { tangent_a: t.tangent_a, tangent_b: t.tangent_b } );
			await this.jobs.pushTrajectories();

		} catch ( e ) {

			this.error( e );

		}

	}

	pushTrajectories() {

		return this.jobs.pushTrajectories();

	}

	downloadResult() {

		return this.player.downloadResult();

	}

	setEasing( text ) {

		this.player.setEasing( text );
		return this;

	}

	setTime( t ) {

		this.player.setTime( t );
		return this;

	}

	// ---- messages -------------------------------------------------------------------------

	/** Shows a note; returns its element (to update or remove it). */
	info( text ) {

		return this.messages.show( text, 'info' );

	}

	warn( text ) {

		return this.messages.show( text, 'warn' );

	}

	/** Shows an error; highlights the feature or patch it names. */
	error( e ) {

		const text = errorText( e );
		this.messages.show( text, 'error' );
		const named = namedElements( e );
		if ( named.feature >= 0 || named.patch >= 0 ) this.netEditor.showNamed( named );
		console.warn( 'polymorph:', text );

	}

	// ---- internals ------------------------------------------------------------------------

	_loop( now ) {

		const dt = Math.min( 0.1, ( now - this._lastFrameTime ) / 1000 );
		this._lastFrameTime = now;
		this.player.tick( dt );
		this.viewA.render();
		this.viewB.render();
		this.viewMorph.render();
		requestAnimationFrame( ( t ) => this._loop( t ) );

	}

	_bindKeys() {

		window.addEventListener( 'keydown', ( e ) => {

			if ( e.target.tagName === 'INPUT' && e.target.type !== 'range' ) return;
			if ( e.key === ' ' && this.player.playable ) {

				e.preventDefault();
				this.player.toggle();

			} else if ( e.key === 'Enter' ) this.netEditor.finishChain();
			else if ( e.key === 'Escape' ) this.netEditor.cancelPending();

		} );

	}

}
