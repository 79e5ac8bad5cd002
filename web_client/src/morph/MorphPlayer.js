// The morph view and the playback controls under Morph: the merged mesh (MorphPatches) the job's
// frames fill, the timeline, play/pause, speed, repeat, easing, the tangent handles and the .glb
// download. Emits
//   'tangents' ( feature, { tangent_a, tangent_b } )  — a tangent handle was dragged
//   'easing' ( text )                                 — the person chose another easing

import { Emitter } from '../app/Emitter.js';
import { $, saveBlob } from '../app/dom.js';
import { parseEasing } from './bezier.js';
import { MorphPatches, splitPayloadByPatch } from './MorphPatches.js';
import { Playback } from './Playback.js';
import { TangentHandles } from './TangentHandles.js';

export class MorphPlayer extends Emitter {

	/**
	 * @param view    the morph Viewport
	 * @param api     the ApiClient (result.glb download)
	 * @param job     () => the current job record, or null (the download is of its revision)
	 * @param report  { error( e ) }: messages on the page
	 */
	constructor( { view, api, job, report } ) {

		super();
		this.view = view;
		this.api = api;
		this.job = job;
		this.report = report;
		this.morph = new MorphPatches();
		view.content.add( this.morph );
		this.handles = new TangentHandles( view );
		view.overlay.add( this.handles );
		this.handles.onChange( ( feature, t ) => this.emit( 'tangents', feature, t ) );
		this.playback = new Playback();
		this.playback.onChange( ( t ) => this._showTime( t ) );
		this._playLabel = undefined; // the play button's text, rewritten only on a change

	}

	get patchCount() {

		return this.morph.patches.size;

	}

	get faceCount() {

		return this.morph.faceCount;

	}

	/** The easing chosen in the sidebar (its text, as PUT trajectories takes it). */
	get easingText() {

		return $( 'easing' ).value;

	}

	/** Whether the play button is enabled (the space key plays only then). */
	get playable() {

		return ! $( 'play' ).disabled;

	}

	// ---- the merged mesh ------------------------------------------------------------------

	/** Empties the view for a new job: no patches, no handles, time 0, controls off, `label` in its title. */
	reset( label = 'run a job to see the merged mesh' ) {

		this.morph.clear();
		this.handles.setFeatures( [] );
		this.playback.pause().seek( 0 );
		this._setPlaybackEnabled( false );
		$( 'info-morph' ).textContent = label;
		this.view.requestRender();

	}

	/** Shows the patches of one decoded stream frame (of `frame.revision`). */
	showFrame( frame, decoded ) {

		for ( const part of splitPayloadByPatch( decoded, frame.patch ) ) this.morph.setPatch( part.patch, frame.revision, part.decoded );
		$( 'info-morph' ).textContent = this.morph.patches.size + ' / ' + frame.patchesTotal + ' patches · ' + this.morph.vertexCount + ' vertices · ' + this.morph.faceCount + ' triangles' + ( frame.revision ? ' · revision ' + frame.revision : '' );
		this.view.requestRender();

	}

	/** Fits the morph view to the merged mesh at A, at B and half way, so it fills the view. */
	frame( direction = null ) {

		const s = this.morph.bounds();
		this.view.radius = s.radius;
		this.view.fitTo( this.morph.fitSets(), direction );
		this.handles.setSize( s.radius * 0.025 );

	}

	/**
	 * The job is done: frame the whole mesh, turn the controls on, point the download link at
	 * `href`, and show tangent handles at `featureEnds` (see NetEditor.featureEnds; null: none).
	 */
	showResult( href, featureEnds ) {

		this.frame();
		this._setPlaybackEnabled( true );
		const link = $( 'download-glb' );
		link.href = href;
		link.classList.remove( 'disabled' );
		this.setHandles( featureEnds );

	}

	/** Points the download link at `href` (a new revision). */
	setDownloadHref( href ) {

		$( 'download-glb' ).href = href;

	}

	setHandles( featureEnds ) {

		if ( ! featureEnds ) return;
		this.handles.setFeatures( featureEnds );
		this.handles.visible = $( 'show-handles' ).checked;

	}

	/** Saves result.glb of the current revision as morph.glb. */
	async downloadResult() {

		const job = this.job();
		if ( ! job || job.state !== 'done' ) throw new Error( 'No finished job to download.' );
		const bytes = await this.api.getResultGlb( job.id, job.revision || undefined );
		saveBlob( new Blob( [ bytes ], { type: 'model/gltf-binary' } ), 'morph-' + job.id.slice( 0, 8 ) + ( job.revision ? '-r' + job.revision : '' ) + '.glb', 5000 );
		return bytes.byteLength;

	}

	// ---- playback -------------------------------------------------------------------------

	setEasing( text ) {

		this.morph.setEasing( parseEasing( text ) );
		this.view.requestRender();
		return this;

	}

	setTime( t ) {

		this.playback.seek( t );
		return this;

	}

	toggle() {

		this.playback.toggle();

	}

	/** Advances playback by `dt` seconds (once per animation frame). */
	tick( dt ) {

		this.playback.tick( dt );
		// Touch the DOM only on a change: rewriting text every frame repaints the page every frame.
		const label = this.playback.playing ? 'Pause' : 'Play';
		if ( this._playLabel !== label ) $( 'play' ).textContent = this._playLabel = label;

	}

	_setPlaybackEnabled( on ) {

		$( 'play' ).disabled = ! on;
		$( 'timeline' ).disabled = ! on;
		if ( ! on ) $( 'download-glb' ).classList.add( 'disabled' );

	}

	_showTime( t ) {

		this.morph.setTime( t );
		$( 'timeline' ).value = String( t );
		$( 'time-label' ).textContent = 't = ' + t.toFixed( 2 );
		this.view.requestRender();

	}

	// ---- controls -------------------------------------------------------------------------

	/** Listens to the download link and the playback controls. */
	bindControls() {

		$( 'download-glb' ).addEventListener( 'click', ( e ) => {

			// Fetch through the API client (it carries the bearer token), then save as a file.
			e.preventDefault();
			this.downloadResult().catch( ( err ) => this.report.error( err ) );

		} );
		$( 'play' ).addEventListener( 'click', () => this.playback.toggle() );
		$( 'timeline' ).addEventListener( 'input', ( e ) => this.playback.seek( parseFloat( e.target.value ) ) );
		$( 'speed' ).addEventListener( 'change', ( e ) => this.playback.setSpeed( parseFloat( e.target.value ) ) );
		$( 'repeat' ).addEventListener( 'change', ( e ) => this.playback.setRepeat( e.target.value ) );
		$( 'easing' ).addEventListener( 'change', ( e ) => {

			this.setEasing( e.target.value );
			this.emit( 'easing', e.target.value );

		} );
		$( 'show-handles' ).addEventListener( 'change', ( e ) => {

			this.handles.visible = e.target.checked;
			this.view.requestRender();

		} );
		return this;

	}

}
