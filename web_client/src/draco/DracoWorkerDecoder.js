// Draco decoding in Web Workers with npm `draco3d` (bundled locally by Vite; no network beyond
// this page's own origin). Serves two callers:
//  - decodeAsync( buffer, request ) for stream frames: plain typed arrays back;
//  - decodeDracoFile( ... ) with the signature GLTFLoader expects of a DRACOLoader, so
//    KHR_draco_mesh_compression primitives of /meshes/{id}/geometry decode here too.

import { BufferAttribute, BufferGeometry, Loader, FileLoader } from 'three';
import decoderJsUrl from 'draco3d/draco_decoder_nodejs.js?url';
import decoderWasmUrl from 'draco3d/draco_decoder.wasm?url';

const PREFIX = 'DracoWorkerDecoder: ';

export class DracoWorkerDecoder extends Loader {

	constructor( manager ) {

		super( manager );
		this.decoderJsUrl = decoderJsUrl;
		this.decoderWasmUrl = decoderWasmUrl;
		this.workerLimit = 2;
		this._workers = [];
		this._libraryPending = null;
		this._nextId = 1;
		this._pending = new Map(); // id -> { resolve, reject, worker }

	}

	setDecoderUrls( jsUrl, wasmUrl ) {

		this.decoderJsUrl = jsUrl;
		this.decoderWasmUrl = wasmUrl;
		return this;

	}

	setWorkerLimit( n ) {

		this.workerLimit = Math.max( 1, n | 0 );
		return this;

	}

	/** Loads a .drc file from a URL and decodes it to a BufferGeometry. */
	load( url, onLoad, onProgress, onError ) {

		const loader = new FileLoader( this.manager );
		loader.setPath( this.path );
		loader.setResponseType( 'arraybuffer' );
		loader.setRequestHeader( this.requestHeader );
		loader.setWithCredentials( this.withCredentials );
		loader.load( url, ( buffer ) => {

			this.parseAsync( buffer ).then( onLoad ).catch( onError || ( ( e ) => console.error( e ) ) );

		}, onProgress, onError );

	}

	/** Decodes a Draco buffer with every attribute that has a metadata name. */
	parse( buffer, onLoad, onError ) {

		this.parseAsync( buffer ).then( onLoad ).catch( onError );

	}

	async parseAsync( buffer ) {

		const result = await this.decodeAsync( buffer, { byMetadata: true, includeAll: true } );
		return DracoWorkerDecoder.toGeometry( result );

	}

	preload() {

		this._initLibrary();
		return this;

	}

	/** GLTFLoader's DRACOLoader entry point. */
	decodeDracoFile( buffer, callback, attributeIDs, attributeTypes, _vertexColorSpace, onError = () => {} ) {

		return this.decodeAsync( buffer, { attributeIDs, attributeTypes } )
			.then( ( result ) => callback( DracoWorkerDecoder.toGeometry( result ) ) )
			.catch( onError );

	}

	/** Decodes in a worker; resolves to { index, attributes[], vertexCount, faceCount }. */
	async decodeAsync( buffer, request = {} ) {

		await this._initLibrary();
		const worker = this._pickWorker();
		const id = this._nextId ++;
		// Copy so that the caller keeps its buffer; the copy is transferred, not cloned.
		const bytes = ArrayBuffer.isView( buffer ) ? buffer.buffer.slice( buffer.byteOffset, buffer.byteOffset + buffer.byteLength ) : buffer.slice( 0 );
		return new Promise( ( resolve, reject ) => {

			this._pending.set( id, { resolve, reject, worker } );
			worker._load ++;
			worker.postMessage( { type: 'decode', id, buffer: bytes, request }, [ bytes ] );

		} );

	}

	/** A decode result as a three.js BufferGeometry (attribute names as given). */
	static toGeometry( result ) {

		const geometry = new BufferGeometry();
		if ( result.index ) geometry.setIndex( new BufferAttribute( result.index, 1 ) );
		for ( const a of result.attributes ) geometry.setAttribute( a.name, new BufferAttribute( a.array, a.itemSize, a.normalized ) );
		return geometry;

	}

	dispose() {

		for ( const w of this._workers ) w.terminate();
		this._workers = [];
		for ( const p of this._pending.values() ) p.reject( new Error( PREFIX + 'disposed' ) );
		this._pending.clear();
		this._libraryPending = null;
		return this;

	}

	_initLibrary() {

		if ( this._libraryPending ) return this._libraryPending;
		const get = async ( url, kind ) => {

			const response = await fetch( url );
			if ( ! response.ok ) throw new Error( PREFIX + 'cannot load the decoder ' + url + ': HTTP ' + response.status );
			return kind === 'text' ? response.text() : response.arrayBuffer();

		};

		this._libraryPending = Promise.all( [ get( this.decoderJsUrl, 'text' ), get( this.decoderWasmUrl, 'binary' ) ] )
			.then( ( [ decoderSource, wasmBinary ] ) => {

				this._decoderSource = decoderSource;
				this._wasmBinary = wasmBinary;

			} );
		return this._libraryPending;

	}

	_pickWorker() {

		if ( this._workers.length < this.workerLimit ) {

			const worker = new Worker( new URL( './draco.worker.js', import.meta.url ), { type: 'module' } );
			worker._load = 0;
			worker.onmessage = ( event ) => this._onMessage( worker, event.data );
			worker.onerror = ( event ) => this._failWorker( worker, new Error( PREFIX + 'worker error: ' + ( event.message || 'unknown' ) ) );
			worker.postMessage( { type: 'init', decoderSource: this._decoderSource, wasmBinary: this._wasmBinary } );
			this._workers.push( worker );
			return worker;

		}

		return this._workers.reduce( ( best, w ) => ( w._load < best._load ? w : best ) );

	}

	_onMessage( worker, message ) {

		const pending = this._pending.get( message.id );
		if ( ! pending ) return;
		this._pending.delete( message.id );
		worker._load --;
		switch ( message.type ) {

			case 'decode':
				pending.resolve( message.result );
				break;
			case 'error':
				pending.reject( new Error( PREFIX + message.error ) );
				break;
			default:
				pending.reject( new Error( PREFIX + 'unexpected message ' + message.type ) );

		}

	}

	_failWorker( worker, error ) {

		for ( const [ id, p ] of this._pending ) {

			if ( p.worker !== worker ) continue;
			this._pending.delete( id );
			p.reject( error );

		}

		worker.terminate();
		this._workers = this._workers.filter( ( w ) => w !== worker );

	}

}
